"""The run folder: its files, atomic writes, and its tables read back (`load_run`). Below
the experiments that write it and the analysis and figures that read it."""
