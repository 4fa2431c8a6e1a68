"""Messages on the wire: the numpy CDR codec of the hot topics, message ⇄ numpy conversion,
the command topics and the hand-over status."""
