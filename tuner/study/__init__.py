"""`tuner study`: the paper's Results section as one command (test cases x optimizers x seeds).

* :mod:`tuner.study.config`: the study YAML (``configs/studies/``) and the campaigns it implies.
* :mod:`tuner.study.schedule`: those campaigns side by side over worker processes, one progress display.
* :mod:`tuner.study.generalise`: the best test-case-3 gains and the baseline flown on the unseen mission.
* :mod:`tuner.study.tables`: every table's numbers (``study.json``) from the campaigns' ``history.jsonl``.
* :mod:`tuner.study.render`: ``report.md``, the PNG figures and ``study.rrd`` from ``study.json``.
* :mod:`tuner.study.runner`: the study directory, its resume, and the order of the steps.
"""
