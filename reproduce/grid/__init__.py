"""Running grids: budgets, experiments, the registry, the runner and its pool, records, plans,
status. May import pbmorl, baselines and envs only: nothing else of reproduce (every other room
builds on it)."""
