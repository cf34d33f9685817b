"""python -m fwcli: the command line."""

from fwcli.cli import main

main()
