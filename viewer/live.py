"""The live view's WebSocket server: the standard channels of :mod:`controller.scene` to Foxglove.

:class:`LiveView` starts a Foxglove WebSocket server with the foxglove-sdk (on 127.0.0.1 unless
``host`` says otherwise), advertises every standard channel with its JSON schema, and
publishes the very bytes the run log writes. It also serves the hand's URDF (as the asset
``package://rh8d/rh8d_<side>.urdf`` and on ``/robot_description``, sent again every
second for clients that connect later) and offers services (e.g. tare, clear-errors) whose
handlers are plain callables.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from types import TracebackType
from typing import Any

from controller.scene import ROBOT_DESCRIPTION, SCHEMAS, robot_description, schema_bytes
from viewer.errors import INSTALL_HINT, ViewerError

#: Where a client reaches the server unless told otherwise, and its default port.
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: How often the URDF is sent again on ``/robot_description``, s (wall clock).
DESCRIPTION_EVERY_S = 1.0
#: The services' request and response schemas (JSON): no arguments in, success and a message out.
_TRIGGER_REQUEST = {"type": "object", "properties": {}}
_TRIGGER_RESPONSE = {"type": "object", "properties": {"success": {"type": "boolean"},
                                                      "message": {"type": "string"}}}


def import_foxglove() -> Any:
    """The foxglove-sdk module, or :class:`ViewerError` saying how to install it."""
    try:
        import foxglove
    except ImportError:
        raise ViewerError(INSTALL_HINT) from None
    return foxglove


def urdf_asset_uri(side: str) -> str:
    """The URI the server answers with the hand's URDF."""
    return f"package://rh8d/rh8d_{side}.urdf"


class LiveView:
    """A running Foxglove WebSocket server publishing the standard channels.

    ``services`` maps a service name to a callable returning a one-line message (it raises
    to report a failure). A context manager: leaving it stops the server.
    """

    def __init__(self, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 urdf: str | None = None, side: str = "right",
                 services: Mapping[str, Callable[[], str]] | None = None,
                 name: str = "rh8d") -> None:
        foxglove = import_foxglove()
        from foxglove import Schema
        from foxglove.websocket import (
            Capability,
            MessageSchema,
            Service,
            ServiceSchema,
        )

        self._context = foxglove.Context()
        self._channels = {
            topic: foxglove.Channel(topic, message_encoding="json", context=self._context,
                                    schema=Schema(name=name_, encoding="jsonschema",
                                                  data=schema_bytes(topic)))
            for topic, (name_, _) in SCHEMAS.items()}
        self._urdf = urdf
        self._urdf_uri = urdf_asset_uri(side)
        self._description = None if urdf is None else robot_description(urdf)
        self._described_at = -DESCRIPTION_EVERY_S
        self._lock = threading.Lock()

        def schema(name_: str, data: dict[str, Any]) -> Any:
            return MessageSchema(encoding="json", schema=Schema(
                name=name_, encoding="jsonschema", data=json.dumps(data).encode()))
        trigger = ServiceSchema("rh8d.Trigger",
                                request=schema("rh8d.TriggerRequest", _TRIGGER_REQUEST),
                                response=schema("rh8d.TriggerResponse", _TRIGGER_RESPONSE))
        offered = [Service(service, schema=trigger, handler=_handler(call))
                   for service, call in (services or {}).items()]
        try:
            self._server = foxglove.start_server(
                name=name, host=host, port=port, context=self._context,
                capabilities=[Capability.Services] if offered else [],
                supported_encodings=["json"], services=offered or None,
                asset_handler=self._asset)
        except Exception as err:  # the SDK raises its own RuntimeError for a taken port
            raise ViewerError(f"cannot start the Foxglove server on {host}:{port}: {err}; "
                              "choose another --foxglove-port (0: any free one) or check "
                              "--host") from None
        self.host = host

    @property
    def port(self) -> int:
        """The port the server listens on (the one chosen when asked for port 0)."""
        return int(self._server.port)

    @property
    def url(self) -> str:
        """What to give Foxglove's "Open connection" (Foxglove WebSocket)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    def _asset(self, uri: str) -> bytes | None:
        return self._urdf.encode() if self._urdf is not None and uri == self._urdf_uri else None

    def publish(self, time_s: float, messages: Sequence[tuple[str, bytes]]) -> None:
        """Send messages of the standard channels, logged at ``time_s`` (the sensor's clock);
        a :data:`controller.scene.SceneListener`."""
        log_time = max(0, round(time_s * 1e9))
        with self._lock:
            for topic, data in messages:
                self._channels[topic].log(data, log_time=log_time)
            now = time.monotonic()
            if self._description is not None and now - self._described_at >= \
                    DESCRIPTION_EVERY_S:
                self._described_at = now
                self._channels[ROBOT_DESCRIPTION].log(self._description, log_time=log_time)

    def close(self) -> None:
        """Stop the server (clients are disconnected)."""
        self._server.stop()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _handler(call: Callable[[], str]) -> Callable[[Any], bytes]:
    """A service handler: the callable's message as the JSON response (its exception, raised
    on, becomes the call's error in the client)."""
    def handle(request: Any) -> bytes:
        return json.dumps({"success": True, "message": call()}).encode()
    return handle
