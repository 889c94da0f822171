"""A person in the loop (issue #8): PBMORL consults a local web page.

Modules: :mod:`~pbmorl.interactive.app` (the command, ``python -m pbmorl.interactive``),
:mod:`~pbmorl.interactive.dm` (the web decision maker, on PBMORL's optional query context),
:mod:`~pbmorl.interactive.server` (127.0.0.1-only HTTP server with a session token),
:mod:`~pbmorl.interactive.page` (the page, no external assets),
:mod:`~pbmorl.interactive.session` (the session directory and resume by deterministic replay),
:mod:`~pbmorl.interactive.lock` (one process per session directory),
:mod:`~pbmorl.interactive.render` (offscreen rollout videos as GIFs).
"""
