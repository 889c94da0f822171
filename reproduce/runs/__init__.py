"""The tools that open stored runs: watch (with its sources and video writer), curves, plot_front.
May import reproduce.grid and reproduce.report (and pbmorl, envs); not go2, bench or entries."""
