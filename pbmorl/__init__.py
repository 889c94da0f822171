"""PBMORL: the method (consultation, preference models, translation, the loop) over the shared core
(:mod:`pbmorl.core`), and the browser page for a real decision maker (:mod:`pbmorl.interactive`)."""
