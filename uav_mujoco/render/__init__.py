"""Offscreen rendering, the fourth layer: the renderer, cameras and overlays (``recording``), smooth
captioned videos (``videos``) and their caption band and montage (``video_layout``). The GL backend
choice itself is ``uav_mujoco.gl``, settled before mujoco is first imported."""
