"""PBMORL and the shared multi-objective core: weights, MOPPO, archive, metrics, interfaces."""
