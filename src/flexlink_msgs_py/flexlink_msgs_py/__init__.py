"""flexlink_msgs_py: the interface of the flexlink suite.

Topic names (:mod:`.topics`), joint/mode/gauge names (:mod:`.names`), QoS profiles
(:mod:`.qos`) and numpy ⇄ message conversions (:mod:`.convert`), defined here and
nowhere else.
"""

from . import convert, names, qos, topics
from .convert import ConversionError

__all__ = ["ConversionError", "convert", "names", "qos", "topics"]
