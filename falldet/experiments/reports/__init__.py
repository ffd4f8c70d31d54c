"""The report writers of a run (results.md tables and plots, transfer and time-to-fall reports) and their one
number formatter."""
