"""The operator's word when the engine has waited long for the person to look still."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from app.engine.episode import Episode


def stillness_text(episode: Episode, waited_s: float) -> str:
    """Why the person does not look still, with the measured noise and the tolerance in use.

    The tracker is blamed only when its noise alone spreads the person wider
    than the tolerance (app.vision.stillness.PreMotion.too_noisy); otherwise
    the person keeps moving (tremor, fidgeting) and a therapist may raise the
    user's stillness tolerance.
    """
    noise = episode.vision.noise_m
    tol_mm = episode.settings.still_m * 1000
    noise_txt = "tracker noise not measured" if noise is None else f"tracker noise {noise * 1000:.0f} mm"
    head = f"The person has not looked still for {waited_s:.0f} s"
    pm = episode.pre_motion
    if pm is not None and pm.too_noisy:
        return (
            f"{head}: {noise_txt}, the stillness tolerance is {tol_mm:.0f} mm: "
            "check the tracker's distance and lighting."
        )
    if not episode.user_stopped:
        why = "they keep moving"
    else:
        why = f"they move by more than the stillness tolerance of {tol_mm:.0f} mm"
    return (
        f"{head}: {why} ({noise_txt}). End the episode, or a therapist can raise "
        "this person's stillness tolerance (tremor)."
    )
