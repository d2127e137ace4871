"""Therapist web console (static assets served by the API) and the viser 3D preview."""
