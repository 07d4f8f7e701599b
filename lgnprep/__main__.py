import sys

from lgnprep.cli import main

sys.exit(main())
