"""Benchmarks and checks: speed benchmarks, the learning, peers and envs checks, PBMORL against RA.
May import reproduce.grid (and pbmorl, baselines, envs); not report, go2, runs or the entry
modules."""
