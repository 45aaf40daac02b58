"""What to run: campaign files, their expansion into runs, run identity."""
