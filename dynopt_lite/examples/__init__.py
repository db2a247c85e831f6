"""Ready-made problems: the oscillator (verification), the suspension, the arm and the gait."""
