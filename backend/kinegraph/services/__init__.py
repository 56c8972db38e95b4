"""The service layer: what routers, jobs and commands do with rows and blobs, without HTTP.

Below the API (``kinegraph.api`` is HTTP only: routing, tokens, request/response schemas, turning
errors into answers) and the jobs, above the database (``kinegraph.db``: tables and sessions);
the core (``kinegraph.motion``) below all of them. import-linter contracts in
``backend/pyproject.toml`` keep it so.

- ``store``: motions and graph versions between their rows and the blob store (motion blobs and
  digests, ``StoredNpz`` slices, a version's files, the orphan sweep);
- ``captures``: a capture's chunks stored once each, its gaps, its state moves (open, finishing,
  finished);
- ``capture_assembly``: a capture's chunks streamed into one motion blob, and the capture row's
  header and chunk references;
- ``chunk_cleanup``: chunk files of finished captures removed, and swept at start-up;
- ``motions``: an uploaded file read into checked motions; a synthetic body dropped again;
- ``publishing``: a share of an animation's current version;
- ``heatmaps``: DistMotion heat maps of a version's motion pairs for the editor;
- ``errors``: ``ServiceError``, a refusal that names the problem (a status and a message code),
  which the API answers as it is.
"""
