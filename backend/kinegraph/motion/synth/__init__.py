"""Synthetic data for tests and benchmarks: skeleton motions (``synthetic``), the actor that puts a
body round a skeleton (``body``) and renders it (``actor``, ``actor_raycast``) before the depth camera
model (``kinegraph.motion.camera``, shared with the depth readers), sensor skeletons corrupted
over it (``corruption``), and the benchmark workloads made from them and from real takes (``workloads``)."""
