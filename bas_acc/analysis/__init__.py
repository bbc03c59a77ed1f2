"""Metrics computed from a log as the reader returns it."""

from bas_acc.analysis.summary import summarize, violation_intervals

__all__ = ["summarize", "violation_intervals"]
