"""lta_sim."""
