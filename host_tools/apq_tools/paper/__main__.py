"""Entry point for ``python -m apq_tools.paper``."""
import sys

from .cli import main

sys.exit(main())
