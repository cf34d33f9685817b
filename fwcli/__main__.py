"""python -m fwcli, and the ``fwcli`` console script: the command line."""

import sys


def main() -> None:
    # The commands import here, so that a Ctrl-C during the import (a second, the CLI's start-up)
    # ends as an interruption, not a traceback.
    try:
        from fwcli.cli import run
    except KeyboardInterrupt:
        print("fwcli: interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(run(sys.argv[1:]))


if __name__ == "__main__":
    main()
