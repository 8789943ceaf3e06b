"""Shipped data: fixed scene sets, default checkpoints, the generated Baxter MJCF."""
