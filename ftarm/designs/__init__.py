"""Ideal fault-tolerant designs: the Givens sweeps, designs for two failures, the nearest design,
the seed paper."""
