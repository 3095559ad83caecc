"""`quatgrasp sweep`: a matrix of runs over base configs, run on local processes or a Dask cluster.

`spec` parses and expands sweep files, `engine` runs the (run, rim point) tasks on a `quatgrasp.workers`
executor and writes each run's folder from the parent process, `results` aggregates the rows, the verdict and the JUnit file, `report`
writes the sweep-level report page.
"""
