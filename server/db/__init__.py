"""Database access: declarative base, column types, engine and transactions."""
