"""Utilities shared by sksew estimators."""

from sksew.utils.discovery import all_estimators

__all__ = ["all_estimators"]
