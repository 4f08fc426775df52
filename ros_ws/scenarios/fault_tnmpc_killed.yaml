description: "Faults: the T-NMPC killed (SIGKILL) mid-balance at 3 s, the LMPC takes over, the T-NMPC restarted at 5 s takes back"
duration_s: 14.0
initial_state: [0.0, 0.05, 0.0, 0.0]
stabilizer: tnmpc
fallback: lmpc                 # a second stabiliser the supervisor hands over to
reference: {type: upright}
pushes: []
seed: 7
faults:
  kills:
    - {node: tnmpc, time_s: 3.0, restart_s: 5.0}
