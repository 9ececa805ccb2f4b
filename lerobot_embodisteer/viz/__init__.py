"""rerun visualisation of episodes and chunks."""
