"""``python -m wheelchair_twin.pipeline.cli`` runs the ``wheelchair-twin`` command."""

import sys

from wheelchair_twin.pipeline.cli.main import main

sys.exit(main())
