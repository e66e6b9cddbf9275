"""Tests of the REST API (app/api)."""
