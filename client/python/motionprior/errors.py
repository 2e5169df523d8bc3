"""The one exception the client raises for a failed call."""

from __future__ import annotations

import grpc


class MotionPriorError(Exception):
    """A call that failed: the gRPC status code and the server's message (docs/api.md, "Errors": an
    INVALID_ARGUMENT message starts with the field path, e.g. "timestamps_s[2]: must be sorted ...").
    Transport failures are UNAVAILABLE or DEADLINE_EXCEEDED with gRPC's own message."""

    def __init__(self, code: grpc.StatusCode, message: str, method: str) -> None:
        super().__init__(f"{method}: {code.name}: {message}")
        self.code = code
        self.message = message
        self.method = method
