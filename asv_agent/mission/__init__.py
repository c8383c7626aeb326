"""The onboard mission service: the asyncio decision loop, its config, log and clock."""
