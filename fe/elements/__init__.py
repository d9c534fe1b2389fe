"""Element libraries: each adds vectorised element arrays to a :class:`fe.ComponentBuilder`."""
