"""``python -m neuroadapt``: the command line."""

from neuroadapt.cli import main

if __name__ == "__main__":
    main()
