"""bedscan's data: bed specs (``beds/``), the paper's reference tables
(``reference/``) and sample section photographs (``samples/``).

In the repository this is the ``data/`` folder; an installed wheel carries it
as the package ``bedscan_data``. ``compare.data_dir()`` returns its path.
"""
