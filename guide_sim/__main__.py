import sys

from guide_sim.cli import main

sys.exit(main())
