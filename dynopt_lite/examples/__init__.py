"""Ready-made problems: the oscillator (verification), the suspension, the arm and the gait.

Each example module defines its record ``EXAMPLE`` (:class:`~dynopt_lite.examples.registry.Example`);
the lines below register them, in the order the command line lists them. A new example is one
module and one line here.
"""

from . import arm, gait, oscillator, suspension
from .registry import EXAMPLES, Example, Parameter, example_of, get_example, register, unregister

register(suspension.EXAMPLE)
register(arm.EXAMPLE)
register(gait.EXAMPLE)
register(oscillator.EXAMPLE)

__all__ = ["EXAMPLES", "Example", "Parameter", "example_of", "get_example", "register", "unregister"]
