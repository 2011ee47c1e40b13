"""Scene drawing shared by the console's pages: Baxter, the person, grid, goals, path, constraints."""

from app.ui.scene.view import SceneView, wxyz

__all__ = ["SceneView", "wxyz"]
