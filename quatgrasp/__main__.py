from quatgrasp.cli import app

app()
