# Two entry points for a newcomer: `make demo` and `make test` (each sets up .venv/ first).
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test bench clean-venv

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e '.[dev,cluster]'
	touch $(STAMP)

# A short real tuning campaign (GWO, 60 flights of the composite mission in turbulence, two
# SITL processes the tuner starts itself, over MAVLink); prints where the run's rerun recording is.
demo: $(STAMP)
	$(PY) -m tuner run --config configs/campaigns/demo.yaml

# Two pytest workers (pytest-xdist), whole files per worker: module fixtures (the Ray cluster, the
# study) are built once per file and the single-threaded tests fill both cores; then the tests with
# wall-clock limits (marker wallclock: start-up, pacing, --help), alone so the other worker can't slow them.
test: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile -m "not wallclock" tests
	$(PY) -m pytest -q -m wallclock tests

bench: $(STAMP)
	$(PY) benchmarks/bench_simulation.py

clean-venv:
	rm -rf $(VENV)
