"""Baxter's screen: what it shows the person, drawn as an image and served as a page.

The person being dressed sees only Baxter's screen (DESIGN section 1). The
same prompt appears three ways, from one :class:`ScreenState`:

- as a 1024 x 600 image (:func:`render_prompt`) on the robot model's head
  display in the 3D view and on a real Baxter's display;
- as a web page for a monitor that faces the person (:class:`ScreenServer`
  serves ``static/screen/`` and pushes each new prompt to it);
- as text in the operator's console.

Fonts and direction icons live in the top-level ``static/`` folder, so the
page and the image use the same letters and the same arrows. No viser here.
"""

from app.screen.render import render_prompt
from app.screen.server import ScreenServer
from app.screen.state import ScreenState

__all__ = ["ScreenServer", "ScreenState", "render_prompt"]
