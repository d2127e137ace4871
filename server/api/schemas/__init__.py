"""Request and response bodies: ``XCreate`` comes in, ``XPublic`` goes out."""
