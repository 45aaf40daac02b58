"""What is measured on a configuration (SPEC §1.7-1.8, §2.6): plain functions and small
compute classes over arrays, usable inside a run and on a saved configuration."""
