"""sysid.significance: no gain is not significant, a large held-out gain is."""

from __future__ import annotations

import numpy as np

from soft_model.sysid.significance import significance


def test_verdicts() -> None:
    rng = np.random.default_rng(5)
    r0 = rng.normal(0, 1, 3000)
    e0 = rng.normal(0, 1, 1000) ** 2
    ok, ev = significance(r0, r0.copy(), 4, 5, e0, e0.copy(), 50)
    assert not ok and ev["heldout_reduction"] == 0.0 and "not significant" in ev["verdict"]
    ok, ev = significance(r0, 0.5 * r0, 4, 5, e0, 0.25 * e0, 50)
    assert ok and abs(ev["heldout_reduction"] - 0.5) < 1e-12 and ev["verdict"] == "significant"
    # the same gain bought with 2000 parameters is not worth it (BIC, F-test)
    ok, ev = significance(r0, 0.99 * r0, 4, 2004, e0, 0.98 * e0, 50)
    assert not ok and "BIC" in ev["verdict"]
