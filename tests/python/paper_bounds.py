"""The paper's section 7 bounds, and the fixtures' own, on one run's controller outputs: shared
by every importer that runs the paper's scenarios (fmpy's simulate_ssp, libcosim)."""

import math

import numpy as np


def check(s, t, pos, rot, pen, status, stop):
    """Asserts the bounds of scenario `s` (its JSON) on a run cut at `stop` seconds.

    `t` the sample times; `pos`, `rot`, `pen` the controller's `err.pos`, `err.rot`,
    `wall.penetration`; `status` its status word.
    """
    t, pos, rot, pen = (np.asarray(x, dtype=float) for x in (t, pos, rot, pen))
    status = np.asarray(status).astype(int)
    assert len(t) >= round(stop / s["step"])
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(rot)) and np.all(np.isfinite(pen))
    assert not np.any(status & 1), "no non-finite input reached the controller"
    m = s["metrics"]
    after = t >= m["settle"] - 1e-12
    # Section 7: "the maximum error in translation and orientation are less than 5 mm and 5
    # degrees" (the fixtures beyond the paper are held to the same tracking bound).
    tracking = m.get("tracking") or {"max_pos": 0.005, "max_rot_deg": 5.0}
    assert np.max(pos[after]) < tracking["max_pos"], np.max(pos[after])
    assert np.max(rot[after]) < math.radians(tracking["max_rot_deg"]), math.degrees(np.max(rot[after]))
    if m.get("boundary") is not None:
        b = m["boundary"]
        # The run starts beyond the boundary, the wall brings the point inside and keeps it there.
        early = t < 0.010
        k0 = int(np.argmax(np.where(early, pen, -1.0)))
        assert pen[k0] >= b["start_outside"], pen[k0]
        inside = np.nonzero(pen[k0:] <= b["tolerance"])[0]
        assert len(inside) > 0, "the boundary is never reached"
        k = k0 + int(inside[0])
        assert t[k] <= b["reach_within"], t[k]
        assert np.all(pen[k:] <= b["tolerance"]), np.max(pen[k:])
    press = (m.get("fixture") or {}).get("penetration")
    if press is not None:
        # Pushing with F against the wall's K1 holds the stick's image F / K1 deep.
        later = t >= m["fixture"]["from"] - 1e-12
        want = press["force"] / press["k1"]
        assert abs(np.median(pen[later]) - want) <= press["tolerance"] * want, np.median(pen[later])
