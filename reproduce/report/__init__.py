"""Records into outputs: scoring, tables, figures, cell policies, the paper's values, the verdict.
May import reproduce.grid (and pbmorl, baselines, envs); not go2, bench, runs or entry modules."""
