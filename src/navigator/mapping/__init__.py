"""The local map: history of what the sensors saw."""
