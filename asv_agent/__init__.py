"""asv-agent: onboard mission service and research tools for lake-patrolling surface vehicles."""

__version__ = "0.1.0"
