"""Database layer: tables (``models``), engine, sessions and migrations (``session``).

Nothing else: what is stored in the blob store and the work around rows (capture assembly,
publishing, ...) is the service layer's (``kinegraph.services``); the API's request and response
schemas are ``kinegraph.api.schemas``.
"""
