"""lerobot-embodisteer."""
