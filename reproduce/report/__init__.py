"""Records into outputs: scoring, tables, figures, cell policies, the paper's values and the
verdict. May import reproduce.grid (and pbmorl, baselines, envs); not go2, bench, runs or the entry
modules."""
