import sys

from synthglass.cli import main

sys.exit(main())
