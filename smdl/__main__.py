"""``python -m smdl`` runs the same entry point as the ``smdl`` console script."""

from smdl.entry import main

if __name__ == "__main__":
    main()
