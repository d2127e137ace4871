"""Alembic migrations of the service database (run by ``exo up`` and ``exo migrate``)."""
