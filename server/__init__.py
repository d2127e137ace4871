"""Service: REST API, database, job queue, worker and the `exo` command line."""
