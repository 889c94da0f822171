"""Peer algorithms reimplemented on the suite's shared MOPPO core."""
