"""``python -m wetshear``: the ``wetshear`` command line."""

from wetshear.cli import main

if __name__ == "__main__":  # pragma: no cover
    main(prog_name="wetshear")
