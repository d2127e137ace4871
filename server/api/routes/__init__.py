"""One router per resource, mounted under ``/api/v1`` by :mod:`server.api.app`."""
