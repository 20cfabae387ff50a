"""Every fact about the suite's robots, in one room at the bottom (DESIGN §2)."""
