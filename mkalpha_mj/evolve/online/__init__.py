"""Nordin and Banzhaf's on-line evolution, simulated (paper section 6)."""
