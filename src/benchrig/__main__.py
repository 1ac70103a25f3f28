"""`python -m benchrig` runs the command-line interface."""

from benchrig.cli import main

if __name__ == "__main__":
    main()
