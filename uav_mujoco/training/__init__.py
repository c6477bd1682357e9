"""The run machinery, the last layer: the curriculum (``curriculum``), resumable run state
(``run_state``), what a run prints and draws (``reporting``, ``plots``), recipes and their runs
(``recipe``, ``recipe_run``), the main job's closing table (``comparison``), sweeps (``sweep_config``,
``sweep_report``) and the process settings of a training run (``threads``, ``allocator``)."""
