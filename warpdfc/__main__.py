"""``python -m warpdfc`` = the ``warpdfc`` command."""
import sys

from warpdfc.cli import main

sys.exit(main())
