"""optim: pumping-cycle trajectory planning on the simplified planar point-mass model (SPEC §7)."""
