"""The hand seen live in Foxglove: the run log's standard-schema channels on a WebSocket server.

Optional extra ``view`` (foxglove-sdk). The server listens only when asked, on 127.0.0.1
unless told otherwise.
"""
