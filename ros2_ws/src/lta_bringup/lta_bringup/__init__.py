"""lta_bringup."""
