"""Analyses beyond the paper: the sensitivity study behind paper_controller(), robustness campaigns."""
