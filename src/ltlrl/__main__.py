import sys

from ltlrl.cli import main

sys.exit(main())
