import sys

from fmcc.cli import main

sys.exit(main())
