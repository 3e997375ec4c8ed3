"""lta_estimator."""
