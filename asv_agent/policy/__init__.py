"""Policies: anything that ranks the 8 actions from best to worst for a visit history."""
