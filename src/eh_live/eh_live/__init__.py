"""eh-live: the loop's decimated views over the Foxglove WebSocket protocol, live from DDS or from a bag."""

__version__ = "0.2.0"
