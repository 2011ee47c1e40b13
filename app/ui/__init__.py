"""The viewer layer: the only package that imports viser (scene, run); ``screen`` is pure OpenCV."""
