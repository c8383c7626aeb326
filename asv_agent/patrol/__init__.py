"""The patrolling model of SPEC.md, implemented once: visit history, reward, states, metrics.

Shared by the simulator, the trainers, the evaluator, replay and the onboard daemon.
"""
