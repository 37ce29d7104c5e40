# Force-feedback grasp controller: the pure law, its state machine and the loop that runs it.
"""controller: the paper's force-feedback synergy controller."""
