"""`quatgrasp sweep`: a matrix of runs over base configs, run on local processes or a Dask cluster.

`spec` parses and expands sweep files, `executors` runs (run, rim point) tasks, `engine` writes each run's
folder from the parent process, `results` aggregates the rows, the verdict and the JUnit file, `report`
writes the sweep-level report page.
"""
