"""Hill climbing over controller tables."""
