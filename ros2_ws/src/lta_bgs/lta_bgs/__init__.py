"""lta_bgs."""
