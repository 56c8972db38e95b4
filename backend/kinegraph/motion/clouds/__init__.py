"""Point clouds (docs/clouds.md): skeletons measured against their clouds (``fit_error``,
its kernels ``fit_kernels``) and repaired by exemplars (``fitting``, its pose index ``exemplar_index``),
clouds deformed to follow spliced skeletons (``deform``, Embedded Deformation, with its graph
``deform_graph``, its solver ``deform_ldl`` and ``deform_splices`` for a graph's splices), cloud figures
(``cloud_metrics``), clouds mapped from their files a frame range at a time (``streamed``) and the
sorted top-k insert two of the kernels share (``topk``)."""
