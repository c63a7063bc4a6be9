import sys

from armswing_mj.cli import main

sys.exit(main())
