"""The Go2's experiments, tables, figures' renders, policies and GIFs, and its walking check.
May import reproduce.grid, reproduce.report and reproduce.runs; not bench or the entry modules."""
