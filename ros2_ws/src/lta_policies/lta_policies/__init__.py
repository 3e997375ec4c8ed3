"""lta_policies."""
