"""Participants, study sessions and trials in SQLite; statistics and paper-style reports."""
