import sys

from arakne.game.cli import main

sys.exit(main())
