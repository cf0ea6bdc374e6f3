"""A state module that calls ``sys.exit(7)`` when imported."""

import sys

sys.exit(7)
