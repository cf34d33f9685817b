"""The fwcli command line: a thin typer layer over the fwcli library."""
