"""The OCP job queue: leased claims, heartbeats, results, and the worker that runs jobs."""
