import sys

from bedscan.cli import main

sys.exit(main())
