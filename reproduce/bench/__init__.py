"""Benchmarks and checks: speed, the learning, peers and envs checks, PBMORL against RA, physics.
May import reproduce.grid (and pbmorl, baselines, envs); not report, go2, runs or entry modules."""
