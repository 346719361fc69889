"""The dual-plane mathematics: wrench cones, the sensor box, contact domains (Props. 1-5)."""
