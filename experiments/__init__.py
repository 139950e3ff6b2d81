"""Runnable benchmarks, reports and the ``ejgym`` command line: the top of the house, imported by nothing."""
