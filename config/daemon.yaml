# antplan daemon configuration (antplan daemon --config config/daemon.yaml).
# Relative paths are relative to this file's folder.

# The HTTP API. Binding to anything but a loopback address (127.0.0.1, ::1) requires
# bearer_token; the daemon refuses to start otherwise.
listen: 127.0.0.1
port: 8750
# bearer_token: "change-me-to-a-long-random-string"   # then: Authorization: Bearer <token>

# Terrain grids by name: loaded once at start, shared by every job, reloaded when the file changes.
# A mission names one with `terrain: paper-30x30` (or gives a path, relative to missions_dir).
terrains:
  paper-30x30: ../terrain/paper-30x30.yaml
  paper-10x10: ../terrain/paper-10x10.yaml

# Vehicles the daemon keeps a MAVLink 2 link to (heartbeats both ways; lost after
# heartbeat_timeout_s without one). Start one with: antplan sim --fly --listen udpin:127.0.0.1:14560
vehicles:
  - name: sim1
    endpoint: udpout:127.0.0.1:14560
    target_system: 1
    # signing_key_file: keys/sim1.key
    # stop_latency_s: 1             # an in-flight re-plan's link latency (2+ over a radio)

heartbeat_timeout_s: 3
# The interlock: a job whose vehicle is armed waits (`held`) until it disarms, at most this long,
# then fails with nothing uploaded. A mission with `in_flight: replace` is uploaded anyway.
held_timeout_s: 1800
# A job's planner stops after this long, counted from when it starts planning (the job fails with
# the reason).
plan_time_limit_s: 60
# Jobs planning at once (default: the cores); the others wait `queued`, in line (queue_position).
# plan_workers: 2

# Job records (one JSON file per job, written atomically) survive restarts here.
state_dir: ../target/antplan-daemon/state
# Mission files dropped here are planned and uploaded once per content (SHA-256); the result of
# x.yaml goes to x.yaml.result.json.
watch_dir: ../target/antplan-daemon/watch
# A watched file is read once its size, mtime and inode have not changed for this long (write it as a
# dotfile, *.tmp or *.part, or elsewhere on the same filesystem, then rename it into place).
watch_settle_s: 2
# Relative `terrain:` paths of submitted missions resolve against this folder.
missions_dir: ../missions
# Whether a submitted mission may name a terrain file (a regular file under missions_dir, watch_dir
# or a configured terrain's folder, symlinks resolved); false: configured terrain names only.
terrain_files: true

log_format: text   # text | json
