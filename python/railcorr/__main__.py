"""``python -m railcorr`` is the same as the ``railcorr`` command."""

import sys

from railcorr.cli import main

sys.exit(main())
