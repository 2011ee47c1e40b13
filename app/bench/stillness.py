"""``python -m app bench stillness``: halt latency after a real move, and false moves of a still person.

Seeded, through the real vision pipeline: the simulated user's camera-frame
tracker frames (noise, sway, tremor of ``app.simuser.noise``) of a still
person, seated and standing, at trunk noise 6, 9, 12 and 15 mm (elbows,
knees, hands and feet scaled alike: 8/6 and 15/6 of it), judged by

- ``paper``: today's detector before this change, the paper's rule on raw
  joints with the fixed epsilon (4 cm, 10 degrees);
- ``noise-aware``: the default pipeline (filtered joints, thresholds scaled
  by the measured noise floor, the onset test, the matched test on the head,
  the arms and the trunk).

Per level and detector:

- ``false_moving_per_min``: "user moving" transitions of a still person
  after the first 10 s (the noise floor is being measured before that);
- ``noise_mm``: the noise the pipeline measured (head and torso);
- ``pre_motion_still``: share of frames the pre-motion test (0.4 s, the
  default tolerance 25 mm) passes;
- per move (added to the noisy frames 12 s in, min-jerk): ``latency`` in
  frames from the move's start to the "user moving" transition, median,
  95th percentile and max over the seeds, and ``missed``: moves not seen
  within 2 s. The engine halts the arm on the frame of that transition
  (``Episode._on_user_transition``), so this is the halt latency.

Moves: ``head_3cm`` the head joint 3 cm towards the robot and down in 0.3 s
(a lean of the head); ``arm_12cm`` the right hand 12 cm up and the elbow 6 cm
in 0.6 s (the simulated fidget's arm raise); ``shift_6cm`` and
``shift_12cm`` every joint sideways in 0.6 and 1.0 s (the fidget's shift).

``--write-profiles DIR`` writes the profiles of the table1 figures (seated
and standing, each noise level) as TOML files extending the shipped ones.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from app.clock import SimulatedClock
from app.errors import InvalidInputError, UnknownNameError
from app.simuser import calibration as cal
from app.simuser.profile import UserProfile, load_profile, profile_path
from app.simuser.user import SimulatedUser
from app.skeleton import JOINT_INDEX, JOINT_NAMES
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline, VisionSettings

LEVELS_MM = (6, 9, 12, 15)
POSTURES = {"seated": "tall_wheelchair", "standing": "tall"}
DETECTORS = {
    "paper": VisionSettings(filter_alpha=None, stillness=None),
    "noise-aware": VisionSettings(),
}
MOVE_AT_S = 12.0  # [s] after the start: the noise floor is measured by then
MISS_AFTER_S = 2.0  # [s] a move not seen by then is missed
WARMUP_S = 10.0  # [s] false moves are counted after this
_H, _RE, _RH = JOINT_INDEX["head"], JOINT_INDEX["right_elbow"], JOINT_INDEX["right_hand"]
_LEAN = np.array([-0.8, 0.0, -0.6])  # towards the robot and down


def _offsets(kind: str) -> tuple[np.ndarray, float]:
    """(15, 3) world offset at the end of a move, and its duration [s]."""
    d = np.zeros((len(JOINT_NAMES), 3))
    if kind == "head_3cm":
        d[_H] = 0.03 * _LEAN
        return d, 0.3
    if kind == "arm_12cm":
        d[_RH, 2], d[_RE, 2] = 0.12, 0.06
        return d, 0.6
    if kind == "shift_6cm":
        d[:, 1] = 0.06
        return d, 0.6
    if kind == "shift_12cm":
        d[:, 1] = 0.12
        return d, 1.0
    raise UnknownNameError("move", kind, ("head_3cm", "arm_12cm", "shift_6cm", "shift_12cm"))


MOVES = ("head_3cm", "arm_12cm", "shift_6cm", "shift_12cm")


def noisy_profile(base: UserProfile, trunk_m: float) -> UserProfile:
    """``base`` with tracker noise ``trunk_m`` on the trunk, limbs and hands scaled as the shipped noise."""
    return replace(
        base,
        name=f"{base.name}_noise{round(trunk_m * 1000)}mm",
        noise_sd_m=trunk_m,
        limb_noise_sd_m=trunk_m * cal.LIMB_NOISE_SD_M / cal.NOISE_SD_M,
        hand_noise_sd_m=trunk_m * cal.HAND_NOISE_SD_M / cal.NOISE_SD_M,
    )


def write_profiles(folder: str | Path) -> list[Path]:
    """The figures' profiles as TOML files (``<base>_noise<N>mm.toml``) extending the shipped ones."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for base in POSTURES.values():
        for mm in LEVELS_MM:
            p = noisy_profile(load_profile(base), mm / 1000)
            path = out / f"{p.name}.toml"
            path.write_text(
                f'extends = "{profile_path(base)}"\nname = "{p.name}"\n\n[tracking]\n'
                f"noise_sd_m = {p.noise_sd_m:.4f}\nlimb_noise_sd_m = {p.limb_noise_sd_m:.4f}\n"
                f"hand_noise_sd_m = {p.hand_noise_sd_m:.4f}\n",
                encoding="utf-8",
            )
            paths.append(path)
    return paths


def _frames(profile: UserProfile, seed: int, duration_s: float, move: str | None) -> list[dict[str, Any]]:
    """Camera-frame tracker dicts of a still person, with ``move`` added from MOVE_AT_S."""
    camera = load_camera()
    user = SimulatedUser(profile, camera, seed=seed, clock=SimulatedClock())
    frames = user.frames_until(duration_s)
    if move is None:
        return frames
    d_world, dur = _offsets(move)
    R_cw = camera.T_world_camera.rotation.T
    d_cam = d_world @ R_cw.T
    for f in frames:
        u = min(max((f["t"] - MOVE_AT_S) / dur, 0.0), 1.0)
        s = u**3 * (10 - 15 * u + 6 * u * u)  # min-jerk
        if s > 0:
            for i, name in enumerate(JOINT_NAMES):
                f["joints"][name] = [a + s * b for a, b in zip(f["joints"][name], d_cam[i], strict=True)]
    return frames


def _run(
    frames: list[dict[str, Any]], settings: VisionSettings
) -> tuple[VisionPipeline, list[tuple[float, str]], list[bool]]:
    vp = VisionPipeline(load_camera(), settings)
    transitions: list[tuple[float, str]] = []
    pre: list[bool] = []  # the pre-motion test's answers (only the noise-aware detectors have it)
    for f in frames:
        upd = vp.process(f)
        transitions += [(tr.t, tr.state) for tr in upd.transitions if tr.part == "user"]
        if f["t"] > WARMUP_S:
            pm = vp.pre_motion(0.4, 0.025)
            if pm is not None:
                pre.append(pm.still)
    return vp, transitions, pre


def _latency(transitions: list[tuple[float, str]]) -> float | None:
    """Frames from the move's start to the first "moving" after it; None if the user was not stopped then."""
    before = [s for t, s in transitions if t < MOVE_AT_S]
    if not before or before[-1] != "stopped":
        return None
    after = [t for t, s in transitions if t >= MOVE_AT_S and s == "moving"]
    if not after or after[0] - MOVE_AT_S > MISS_AFTER_S:
        return math.inf
    return round((after[0] - MOVE_AT_S) * cal.FPS)


def bench_level(base: str, mm: int, seeds: int, still_s: float) -> dict[str, Any]:
    profile = noisy_profile(load_profile(base), mm / 1000)
    out: dict[str, Any] = {}
    still = _frames(profile, 1000, still_s, None)
    for name, settings in DETECTORS.items():
        vp, tr, pre = _run(still, settings)
        moves_false = sum(1 for t, s in tr if s == "moving" and t > WARMUP_S)
        row: dict[str, Any] = {"false_moving_per_min": round(moves_false / ((still_s - WARMUP_S) / 60), 2)}
        if vp.noise_m is not None:
            row["noise_mm"] = round(vp.noise_m * 1000, 1)
        if pre:
            row["pre_motion_still"] = round(float(np.mean(pre)), 2)
        for move in MOVES:
            lat = []
            not_stopped = 0
            for seed in range(seeds):
                _, tr_m, _ = _run(_frames(profile, seed, MOVE_AT_S + MISS_AFTER_S + 0.5, move), settings)
                x = _latency(tr_m)
                if x is None:
                    not_stopped += 1
                else:
                    lat.append(x)
            seen = [x for x in lat if math.isfinite(x)]
            row[move] = {
                "median": float(np.median(seen)) if seen else None,
                "p95": float(np.percentile(seen, 95)) if seen else None,
                "max": max(seen) if seen else None,
                "missed": len(lat) - len(seen),
                "not_stopped_at_start": not_stopped,
                "moves": seeds,
            }
        out[name] = row
    return out


def main(args: argparse.Namespace) -> int:
    if getattr(args, "write_profiles", None):
        for p in write_profiles(args.write_profiles):
            print(p)
        return 0
    if args.seeds < 1:  # else a table of dashes, as if measured
        raise InvalidInputError(f"--seeds must be >= 1; got {args.seeds}")
    seeds, still_s = (4, 30.0) if args.quick else (args.seeds, 120.0)
    levels = (6, 12) if args.quick else LEVELS_MM
    postures = {"seated": POSTURES["seated"]} if args.quick else POSTURES
    result = {
        posture: {f"{mm}mm": bench_level(base, mm, seeds, still_s) for mm in levels}
        for posture, base in postures.items()
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(table(result))
    return 0


def table(result: dict[str, Any]) -> str:
    lines = [
        "halt latency [frames at 30 Hz] from a move's start to 'user moving': median / p95 / max (missed)",
        f"{'posture':<9} {'noise':>5} {'detector':<12} {'false/min':>9} {'noise':>6} "
        + " ".join(f"{m:>17}" for m in MOVES),
    ]
    for posture, levels in result.items():
        for level, dets in levels.items():
            for det, row in dets.items():
                cells = []
                for m in MOVES:
                    c = row[m]
                    lat = "-" if c["median"] is None else f"{c['median']:.0f}/{c['p95']:.0f}/{c['max']:.0f}"
                    cells.append(f"{lat} ({c['missed']})".rjust(17))
                noise = f"{row['noise_mm']:.1f}" if "noise_mm" in row else "-"
                lines.append(
                    f"{posture:<9} {level:>5} {det:<12} {row['false_moving_per_min']:>9.2f} {noise:>6} "
                    + " ".join(cells)
                )
    return "\n".join(lines)
