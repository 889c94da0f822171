"""Running grids: budgets, experiments, registry, runner and pool, records, plan, status, the CLI.
May import pbmorl, baselines and envs only, nothing else of reproduce (the rooms build on it)."""
