from ros_ws.cli import run

run()
