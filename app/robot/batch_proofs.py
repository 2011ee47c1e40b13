"""Which collision scene may check each configuration of a batch: proofs in compiled code.

For every configuration of a batch (the dense samples of a segment) the kernel
places the spheres covering the arm (:mod:`app.robot.arm_spheres`) by forward
kinematics of the z-joint chain, then proves what it can:

- clear of the person: every sphere of an object that may touch the person is
  above the person's height map (:mod:`app.robot.above_person`);
- clear of a group of fixed robot parts (the other arm, the head): every
  sphere misses the group's axis-aligned box, i.e. lies beyond one of its
  faces grown by the sphere's radius.

Scene 0 is the full scene (nothing proven about the person); scene 1 + m the
scene without the person and without the groups whose bits are set in m
(:mod:`app.robot.light_scenes`). ~0.3 us a configuration for Baxter's ~37
spheres, against ~4 us in numpy.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from app.robot.above_person import column_top
from app.robot.batch_fk import chain_step


@njit(cache=True)
def scene_indices(  # type: ignore[no-untyped-def]  # numba types it
    Q, Rj, tj, joint, local, radii, person, has_person, R_ob, t_ob, top, origin, inv_res, box_lo, box_hi, out
):  # pragma: no cover (compiled)
    """Fill out (N,) with the scene of each row of Q (N, n) (see the module docstring).

    Rj (n, 3, 3), tj (n, 3): the joints' fixed placements; joint (K,), local (K, 3), radii (K,):
    the spheres; person (K,) bool: spheres that must be above the person; R_ob, t_ob: base ->
    octree frame; top, origin, inv_res: the height map; box_lo, box_hi (G, 3): the groups' boxes.
    """
    n_rows, n = Q.shape
    n_groups = box_lo.shape[0]
    Rs = np.empty((n, 3, 3))
    ps = np.empty((n, 3))
    T = np.empty((3, 3))
    clear = np.empty(n_groups, dtype=np.bool_)
    R = np.empty((3, 3))
    p = np.empty(3)
    for row in range(n_rows):
        R[:, :] = 0.0
        R[0, 0] = R[1, 1] = R[2, 2] = 1.0
        p[:] = 0.0
        for j in range(n):
            chain_step(R, p, T, Rj, tj, j, Q[row, j])
            for r in range(3):
                Rs[j, r, 0], Rs[j, r, 1], Rs[j, r, 2] = R[r, 0], R[r, 1], R[r, 2]
                ps[j, r] = p[r]
        above = True
        clear[:] = True
        for k in range(local.shape[0]):
            j = joint[k]
            x = ps[j, 0] + Rs[j, 0, 0] * local[k, 0] + Rs[j, 0, 1] * local[k, 1] + Rs[j, 0, 2] * local[k, 2]
            y = ps[j, 1] + Rs[j, 1, 0] * local[k, 0] + Rs[j, 1, 1] * local[k, 1] + Rs[j, 1, 2] * local[k, 2]
            z = ps[j, 2] + Rs[j, 2, 0] * local[k, 0] + Rs[j, 2, 1] * local[k, 1] + Rs[j, 2, 2] * local[k, 2]
            rad = radii[k]
            if has_person and person[k]:
                ox = R_ob[0, 0] * x + R_ob[0, 1] * y + R_ob[0, 2] * z + t_ob[0]
                oy = R_ob[1, 0] * x + R_ob[1, 1] * y + R_ob[1, 2] * z + t_ob[1]
                oz = R_ob[2, 0] * x + R_ob[2, 1] * y + R_ob[2, 2] * z + t_ob[2]
                if not oz - rad > column_top(top, origin, inv_res, ox, oy):
                    above = False
                    break
            for g in range(n_groups):  # (no array views in this loop: each would cost a reference count)
                if clear[g]:
                    clear[g] = (
                        x + rad < box_lo[g, 0] or x - rad > box_hi[g, 0]
                        or y + rad < box_lo[g, 1] or y - rad > box_hi[g, 1]
                        or z + rad < box_lo[g, 2] or z - rad > box_hi[g, 2]
                    )  # fmt: skip
        if not above:
            out[row] = 0
            continue
        mask = 0
        for g in range(n_groups):
            if clear[g]:
                mask |= 1 << g
        out[row] = 1 + mask
