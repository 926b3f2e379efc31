"""BO's study options (configs/studies/paper.yaml): refit every k asks, discrete acquisition; same contract."""
import pickle

import numpy as np

from tuner.optimizers import make_optimizer, restore_optimizer

OPTIONS = {"n_init": 4, "fit_every": 3, "acq_candidates": 64}


def cost(x):
    return float(100 + 1000 * np.sum((x - 0.3) ** 2))


def step(opt, n):
    out = []
    for _ in range(n):
        c = opt.ask(1)
        opt.tell([c[0].id], [cost(c[0].x)])
        out.append(c[0].x)
    return np.array(out)


def test_refits_every_kth_ask_and_resumes_exactly():
    a = make_optimizer("bo", 5, 7, **OPTIONS)
    step(a, 4)  # the initial design
    hypers = []
    for _ in range(6):
        step(a, 1)
        hypers.append({k: v.copy() for k, v in a._hyper.items()})
    changed = [any(not np.array_equal(h[k], p[k]) for k in h) for p, h in zip(hypers, hypers[1:])]
    # GIVEN fit_every 3 THEN the hyperparameters change on every third trust-region ask only
    assert changed == [False, False, True, False, False]
    # WHEN restored from its state THEN it asks what the original asks, inside the unit cube
    b = restore_optimizer(pickle.loads(pickle.dumps(a.state_dict())))
    xa, xb = step(a, 4), step(b, 4)
    np.testing.assert_array_equal(xa, xb)
    assert ((xa >= 0) & (xa <= 1)).all()
    assert a.best.cost < cost(np.full(5, 0.5))
