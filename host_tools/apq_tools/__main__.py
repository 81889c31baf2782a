"""Entry point for ``python -m apq_tools``."""
import sys

from .cli import main

sys.exit(main())
