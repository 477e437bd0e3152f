"""The sensor-layout GA (paper section 3)."""
