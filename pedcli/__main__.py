"""`python -m pedcli` entry point."""

from pedcli.cli import main

if __name__ == "__main__":
    main()
