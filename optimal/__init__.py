"""Optimal-control solvers: the certified reference solutions and bounds that agents are scored against.

Import the solvers from their modules (``optimal.rest_to_rest``, ``optimal.rest_to_rest.discrete``,
``optimal.vsa``); they are built on the physical models of :mod:`envs.models`.
"""
