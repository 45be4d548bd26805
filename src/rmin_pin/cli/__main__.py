import sys

from rmin_pin.cli import main

sys.exit(main())
