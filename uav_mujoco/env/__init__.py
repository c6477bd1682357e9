"""The environment, the third layer: its configuration (``config``), action modes (``actions``,
``moves``), reward terms (``rewards``), the voxel sensor (``sensor``), spawns (``spawn``), the
Gymnasium env (``nav_env``, with ``make_env``), mixtures of permutations (``mixture``) and the
baselines (``policies``: the A* follower; ``baselines``: every baseline by name)."""
