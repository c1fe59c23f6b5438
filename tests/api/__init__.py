"""Tests of the REST API (app.main, app.api): values, fuzzing, faults, hostile input, security defaults."""
