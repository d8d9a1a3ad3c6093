from graspctl.cli import app

app(prog_name="graspctl")
