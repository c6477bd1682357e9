"""The voxel lattice, the first layer: index ↔ position (``grid``), free boxes (``regions``), the
ray-cast occupancy of geoms (``occupancy``), A* and free-region labelling (``planning``), and the
compiled kernels with their switch (``kernels``, ``compiled``). Imports nothing from later layers."""
