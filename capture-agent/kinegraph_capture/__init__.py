"""kinegraph capture agent: record takes at a kiosk and stream them to the kinegraph server.

Modules, from the camera to the server:

- ``sources`` — depth cameras behind one interface (``open``, ``read(timeout_s)``, ``close``,
  ``info``): a Kinect v1 through libfreenect and fakenect dumps, OpenNI2 devices and ``.oni``
  recordings, recorded sequences, a synthetic camera;
- ``trackers`` — where skeletons come from (the source, NiTE2, MediaPipe tracked asynchronously
  with interpolation) or the refusal;
- ``segment``, ``cloud`` — the person's pixels and their camera-space cloud;
- ``chunks`` — wire-format chunk encoding (backend/docs/wire-format.md);
- ``spool`` — the on-disk truth: fsynced chunks and an append-only log per take;
- ``recorder`` — the threads that turn frames into spooled chunks;
- ``uploader`` — resumable upload with retries; ``cli`` — ``kinegraph-capture``;
- ``bench``, ``localserver`` — the throughput and tracked-rate benchmarks and a loopback server;
- ``photo`` — RGB-D frames of a photographed person (tests and the tracked-rate benchmark).

Symbols: F frames, J joints, P points, H x W depth image, (u, v) pixel column and row.
Camera space: metres, x right, y up, z away from the sensor. The agent never imports the
backend (``kinegraph``).
"""
