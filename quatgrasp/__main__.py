from quatgrasp.cli import entry

entry()
