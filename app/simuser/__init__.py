"""The simulated user (DESIGN section 6): a person with hidden limits, tracked like a real one.

Public API::

    from app.simuser import SimulatedUser, load_profile
    user = SimulatedUser(load_profile("tall_wheelchair"), camera, seed=1, clock=SimulatedClock())
    user.show_request(request)            # Baxter's screen
    frames = user.frames_until(t)         # raw DESIGN-section-4 dicts, camera frame, 30 Hz
    truth = user.ground_truth()           # true placement, limits, joints, moving, tracked
"""

from app.simuser.limits import Limit, parse_limit
from app.simuser.profile import UserProfile, available_profiles, load_profile, profile_path
from app.simuser.truth import GroundTruth, Response
from app.simuser.user import SimulatedUser

__all__ = [
    "GroundTruth",
    "Limit",
    "Response",
    "SimulatedUser",
    "UserProfile",
    "available_profiles",
    "load_profile",
    "parse_limit",
    "profile_path",
]
