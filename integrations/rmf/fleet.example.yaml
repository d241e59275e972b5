# The fleet adapter's config: rmf_fleet is EasyFullControl's own (FleetConfiguration.from_config_files reads it),
# mobika is this adapter's (integrations/rmf/config.py). Copy, fill in, keep it 0600 (it holds tokens).
rmf_fleet:
  name: "mobika"
  limits:
    linear: [0.5, 0.6]     # [m/s, m/s²]: [robot] max_linear, max_linear_accel
    angular: [1.5, 2.5]    # [rad/s, rad/s²]
  profile:
    footprint: 0.25        # [m] [robot] radius
    vicinity: 0.6          # [m]
  reversible: false
  battery_system:
    voltage: 24.0          # [V] the e-bike pack
    capacity: 15.0         # [Ah] (360 Wh)
    charging_current: 5.0  # [A] the charger's CC phase
  mechanical_system:
    mass: 25.0             # [kg]
    moment_of_inertia: 5.0 # [kg m²]
    friction_coefficient: 0.22
  ambient_system:
    power: 20.0            # [W] computer, sensors, tablet
  tool_system:
    power: 0.0
  recharge_threshold: 0.20 # [battery] low_percentage
  recharge_soc: 0.9
  publish_fleet_state: 2.0
  account_for_battery_drain: true
  task_capabilities:
    loop: true
    delivery: false
  actions: ["dock", "undock", "guide", "transport", "drinks_round", "reminder"]
  finishing_request: "charge"
  robots:
    mobika_1:
      charger: "mobika_1_charger"
    mobika_2:
      charger: "mobika_2_charger"
  robot_state_update_frequency: 2.0

mobika:
  update_period: 0.5       # [s] between status polls of each robot
  priority: 50             # the robot's task priority of RMF's commands (emergencies, 200, preempt them)
  timeout: 5.0             # [s] per request
  robots:
    mobika_1:
      base_url: "http://mobika-1.local:8080"
      token_env: "MOBIKA_1_TOKEN"       # a tablet-role token; or token: "..."
      charger_dock: "mobika_1_charger"  # the nav graph's dock name of its charger: a navigate there docks
    mobika_2:
      base_url: "http://mobika-2.local:8080"
      token_env: "MOBIKA_2_TOKEN"
      charger_dock: "mobika_2_charger"
  maps:
    L1:                    # RMF's map (level) name
      level: "L1"          # the robots' [map] level (status map.level); default: the key
      robot_map: "care_home"
      reference_coordinates:  # the same points in RMF's building map and in the robot's map [m]
        rmf: [[12.0, -3.0], [12.0, 17.0], [2.0, 17.0], [2.0, -3.0]]
        robot: [[0.0, 0.0], [20.0, 0.0], [20.0, 10.0], [0.0, 10.0]]
