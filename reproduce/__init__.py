"""The paper's tables and figures, and the commands around them (``python -m reproduce.<name>``).

On top: one module per table and figure (``tableN``, ``figN``, over :mod:`reproduce.entry`),
``all``, and a thin module for each other command users call (``watch``, ``status``,
``verdict``, ``paper``, ``check_outputs``, ``plot_front``, ``curves``, ``benchmark``,
``envs_smoke``, ``learning_check``, ``peers_check``, ``pbmorl_vs_ra``, ``go2_walk``). The code
lives in rooms, each importing only those below it: :mod:`reproduce.grid` (running grids),
:mod:`reproduce.report` (records into tables, figures and the verdict), :mod:`reproduce.runs`
(the tools that open stored runs), :mod:`reproduce.go2` (the Go2's tables and renders) and
:mod:`reproduce.bench` (benchmarks and checks, over the grid only).
"""
