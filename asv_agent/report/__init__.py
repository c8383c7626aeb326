"""Reports: descriptions, figures and exports made from scenarios, runs and mission logs.

Drawing needs matplotlib (the `research` extra); it is imported inside the functions that draw,
so that importing this package costs nothing on the boat.
"""
