"""From per-frame cable lengths to hobby-servo pulses, and the servo trajectory CSV."""
