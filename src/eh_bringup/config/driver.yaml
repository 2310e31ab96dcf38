# Real time with the plant in another process (a hardware driver, `--layout driver` or `--layout
# processes`): loaded after <mode>.yaml by eh-bringup and the launch file. The plant applies each command
# a period after the sample it answers at best, so the law predicts over that period (bcsm-hinf
# 'driver', docs/controller.md section 13; offline 0.061 mm RMS one period late against 0.174 mm for
# 'tuned' and 0.195 mm for 'realtime', `python -m eh_bringup.bench delay`).
/**/controller_node:      # /**/: applies in any namespace (the loop runs in /eh)
  ros__parameters:
    controller_preset: driver
