"""Entry point of ``python -m pbmorl.interactive`` (see :mod:`pbmorl.interactive.app`)."""

import sys

from pbmorl.interactive.app import main

sys.exit(main())
