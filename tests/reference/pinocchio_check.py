#!/usr/bin/env python3
"""Reference values for a 6-joint URDF arm from Pinocchio, an independent rigid-body
dynamics implementation, for tests/arm_reference.rs.

    python3 -m venv /tmp/pin && /tmp/pin/bin/pip install pin
    /tmp/pin/bin/python tests/reference/pinocchio_check.py \
        assets/arms/puma560.urdf > tests/reference/puma560_pinocchio.json
    /tmp/pin/bin/python tests/reference/pinocchio_check.py \
        tests/reference/skewed6.urdf > tests/reference/skewed6_pinocchio.json

Pinocchio merges fixed joints into their parent bodies, as teleop::arm does. A continuous
joint has two configuration numbers in Pinocchio (cos, sin); the fixture's q holds the
angle, one number per joint, as teleop uses it.

At STATES random states (numpy's default_rng(SEED): q in [-pi, pi), q' in [-2, 2),
q'' in [-5, 5)) it records, with gravity (0, 0, -9.81) (Pinocchio's and URDF's default):
  M      pinocchio.crba (upper triangle, mirrored)
  C      pinocchio.computeCoriolisMatrix
  C_qd   pinocchio.nonLinearEffects - pinocchio.computeGeneralizedGravity
  G      pinocchio.computeGeneralizedGravity
  tau_id pinocchio.rnea
Floats are written by json (shortest repr that round-trips), so the Rust side reads back
Pinocchio's exact doubles.
"""
import json
import sys

import numpy as np
import pinocchio as pin

SEED = 12
STATES = 20


def pinocchio_q(model, angle):
    """Pinocchio's configuration vector for one angle (or displacement) per joint."""
    q = []
    for joint in model.joints[1:]:
        x = angle[joint.idx_v]
        q += [np.cos(x), np.sin(x)] if joint.nq == 2 else [x]
    return np.array(q)


def main(path):
    model = pin.buildModelFromUrdf(path)
    data = model.createData()
    assert model.nv == 6, f"expected 6 joints, got nv = {model.nv}"
    rng = np.random.default_rng(SEED)
    states = []
    for _ in range(STATES):
        angle = rng.uniform(-np.pi, np.pi, model.nv)
        q = pinocchio_q(model, angle)
        qd = rng.uniform(-2.0, 2.0, model.nv)
        qdd = rng.uniform(-5.0, 5.0, model.nv)
        m = pin.crba(model, data, q).copy()
        m = np.triu(m) + np.triu(m, 1).T
        c = pin.computeCoriolisMatrix(model, data, q, qd).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        nle = pin.nonLinearEffects(model, data, q, qd).copy()
        tau = pin.rnea(model, data, q, qd, qdd).copy()
        states.append({
            "q": angle.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist(),
            "M": m.tolist(), "C": c.tolist(), "C_qd": (nle - g).tolist(),
            "G": g.tolist(), "tau_id": tau.tolist(),
        })
    header = {
        "generator": "tests/reference/pinocchio_check.py",
        "pinocchio_version": pin.__version__,
        "urdf": path,
        "gravity": model.gravity.linear.tolist(),
        "seed": SEED,
    }
    # One state per line: small diffs when the fixture is regenerated.
    out = json.dumps(header)[:-1] + ',\n "states": [\n'
    out += ",\n".join("  " + json.dumps(s) for s in states)
    sys.stdout.write(out + "\n ]}\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "assets/arms/puma560.urdf")
