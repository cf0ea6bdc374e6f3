"""Scripted fake states for the monitor's browser tests (tests/test_monitor_browser.py)."""
