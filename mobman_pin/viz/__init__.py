"""The meshcat viewer: scene, server, animation, export (``mobman viz``)."""

from mobman_pin.viz.viewer import (
    DEFAULT_PORT,
    LOOPBACK,
    MAX_FRAMES,
    MeshcatServer,
    RobotScene,
    ViewerError,
    animate,
    export_html,
    export_pose_html,
    find_chromium,
    live,
    mesh_roots,
    open_viewer,
    robot_for,
    screenshot,
    wheel_angles,
)

__all__ = [
    "ViewerError", "MeshcatServer", "RobotScene", "open_viewer", "animate", "live",
    "export_html", "export_pose_html", "robot_for", "wheel_angles", "screenshot",
    "find_chromium", "DEFAULT_PORT", "LOOPBACK", "mesh_roots", "MAX_FRAMES",
]
