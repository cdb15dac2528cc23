# A starter check-in template, written by `checkin init` from 1 log(s) (foxglove_eip_bridge_2025-07-04_17-53-...).
# It loads and runs as written. Next: enable the signals you want (the commented ones), name
# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).
# Alignment: every signal follows the default rule (docs/template.md, alignment), so none writes a
# tolerance: a measurement is sampled within 5 periods of its own topic (a longer silence is a
# gap: no value there), text, flags, small integers and latched topics hold until they change, a
# one-shot topic is a constant. `hold: true` marks a state the rule would sample (a wide integer,
# a topic logged twice); give a signal `tolerance_s` only to override the rule.
version: 1
experiment: foxglove_tutorials            # the folder foxglove-tutorials
title: "foxglove_tutorials: nightly check-in"

runs:
  path: <real-recordings>/foxglove-tutorials            # the logs are outside the project: an absolute path
  glob: foxglove_eip_bridge_2025-07-04_17-53-27.mcap
  # no metadata record names a variant: each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: foxglove_eip_bridge_2025-07-04_17-53-27        # the variant every other one is compared with

alignment:
  clock: /eip/temperature   # steady, 3143 messages, every 0.408 s, 100% of its log
  method: previous

signals:
  # /eip/temperature (Temperature_data; 3143 messages, every 0.408 s); time-like, not measurements: timestamp
  eip_temperature_value: {topic: /eip/temperature, field: value}   # value (float64)
  # eip_temperature_tag_name: {topic: /eip/temperature, field: tag_name}   # tag_name: text, constant Temperature
  # /eip/pressure (Pressure_data; 3143 messages, every 0.406 s); time-like, not measurements: timestamp
  eip_pressure_value: {topic: /eip/pressure, field: value}   # value (float64)
  # eip_pressure_tag_name: {topic: /eip/pressure, field: tag_name}   # tag_name: text, constant Pressure
  # /eip/flow_rate (Flow_Rate_data; 3143 messages, every 0.403 s); time-like, not measurements: timestamp
  eip_flow_rate_value: {topic: /eip/flow_rate, field: value}   # value (float64)
  # eip_flow_rate_tag_name: {topic: /eip/flow_rate, field: tag_name}   # tag_name: text, constant Flow_Rate
  # /eip/level (Level_data; 3143 messages, every 0.402 s); time-like, not measurements: timestamp
  # eip_level_value: {topic: /eip/level, field: value}   # value: constant 80
  # eip_level_tag_name: {topic: /eip/level, field: tag_name}   # tag_name: text, constant Level
  # /eip/vibration (Vibration_data; 3143 messages, every 0.4 s); time-like, not measurements: timestamp
  eip_vibration_value: {topic: /eip/vibration, field: value}   # value (float64)
  # eip_vibration_tag_name: {topic: /eip/vibration, field: tag_name}   # tag_name: text, constant Vibration
  # /eip/motor_running (Motor_Running_data; 3143 messages, every 0.398 s); time-like, not measurements: timestamp
  # eip_motor_running_value: {topic: /eip/motor_running, field: value}   # value: flag
  # eip_motor_running_tag_name: {topic: /eip/motor_running, field: tag_name}   # tag_name: text, constant Motor_Running
  # /eip/pump_speed (Pump_Speed_data; 3143 messages, every 0.397 s); time-like, not measurements: timestamp
  eip_pump_speed_value: {topic: /eip/pump_speed, field: value}   # value (int64)
  # eip_pump_speed_tag_name: {topic: /eip/pump_speed, field: tag_name}   # tag_name: text, constant Pump_Speed
  # /eip/valve_position (Valve_Position_data; 3143 messages, every 0.396 s); time-like, not measurements: timestamp
  eip_valve_position_value: {topic: /eip/valve_position, field: value}   # value (float64)
  # eip_valve_position_tag_name: {topic: /eip/valve_position, field: tag_name}   # tag_name: text, constant Valve_Position
  # /eip/pump_enable (Pump_Enable_data; 3143 messages, every 0.395 s); time-like, not measurements: timestamp
  # eip_pump_enable_value: {topic: /eip/pump_enable, field: value}   # value: flag
  # eip_pump_enable_tag_name: {topic: /eip/pump_enable, field: tag_name}   # tag_name: text, constant Pump_Enable
  # /eip/emergency_stop (Emergency_Stop_data; 3143 messages, every 0.393 s); time-like, not measurements: timestamp
  # eip_emergency_stop_value: {topic: /eip/emergency_stop, field: value}   # value: flag
  # eip_emergency_stop_tag_name: {topic: /eip/emergency_stop, field: tag_name}   # tag_name: text, constant Emergency_Stop
  # /eip/high_temp_alarm (High_Temp_Alarm_data; 3143 messages, every 0.392 s); time-like, not measurements: timestamp
  # eip_high_temp_alarm_value: {topic: /eip/high_temp_alarm, field: value}   # value: flag
  # eip_high_temp_alarm_tag_name: {topic: /eip/high_temp_alarm, field: tag_name}   # tag_name: text, constant High_Temp_Alarm
  # /eip/low_pressure_alarm (Low_Pressure_Alarm_data; 3143 messages, every 0.392 s); time-like, not measurements: timestamp
  # eip_low_pressure_alarm_value: {topic: /eip/low_pressure_alarm, field: value}   # value: flag
  # eip_low_pressure_alarm_tag_name: {topic: /eip/low_pressure_alarm, field: tag_name}   # tag_name: text, constant Low_Pressure_Alarm
  # /eip/system_status (System_Status_data; 3143 messages, every 0.392 s); time-like, not measurements: timestamp
  # eip_system_status_value: {topic: /eip/system_status, field: value}   # value: constant 1
  # eip_system_status_tag_name: {topic: /eip/system_status, field: tag_name}   # tag_name: text, constant System_Status
  # /eip/error_code (Error_Code_data; 3143 messages, every 0.392 s); time-like, not measurements: timestamp
  # eip_error_code_value: {topic: /eip/error_code, field: value, hold: true}   # value: a state, values 0, 10, 65
  # eip_error_code_tag_name: {topic: /eip/error_code, field: tag_name}   # tag_name: text, constant Error_Code
  # /eip/alarm_count (Alarm_Count_data; 3143 messages, every 0.394 s); time-like, not measurements: timestamp
  # eip_alarm_count_value: {topic: /eip/alarm_count, field: value}   # value (int64)
  # eip_alarm_count_tag_name: {topic: /eip/alarm_count, field: tag_name}   # tag_name: text, constant Alarm_Count
  # /eip/production_count (Production_Count_data; 3143 messages, every 0.396 s); time-like, not measurements: timestamp
  # eip_production_count_value: {topic: /eip/production_count, field: value}   # value (int64)
  # eip_production_count_tag_name: {topic: /eip/production_count, field: tag_name}   # tag_name: text, constant Production_Count
  # /eip/runtime_hours (Runtime_Hours_data; 3143 messages, every 0.397 s); time-like, not measurements: timestamp
  # eip_runtime_hours_value: {topic: /eip/runtime_hours, field: value}   # value: constant 1234.5
  # eip_runtime_hours_tag_name: {topic: /eip/runtime_hours, field: tag_name}   # tag_name: text, constant Runtime_Hours
  # /eip/batch_number (Batch_Number_data; 3143 messages, every 0.398 s); time-like, not measurements: timestamp
  # eip_batch_number_value: {topic: /eip/batch_number, field: value}   # value: constant 1001
  # eip_batch_number_tag_name: {topic: /eip/batch_number, field: tag_name}   # tag_name: text, constant Batch_Number
  # /eip/recipe_number (Recipe_Number_data; 3143 messages, every 0.397 s); time-like, not measurements: timestamp
  # eip_recipe_number_value: {topic: /eip/recipe_number, field: value}   # value: constant 5
  # eip_recipe_number_tag_name: {topic: /eip/recipe_number, field: tag_name}   # tag_name: text, constant Recipe_Number
  # /eip/quality_rating (Quality_Rating_data; 3143 messages, every 0.396 s); time-like, not measurements: timestamp
  # eip_quality_rating_value: {topic: /eip/quality_rating, field: value}   # value: constant 95.5
  # eip_quality_rating_tag_name: {topic: /eip/quality_rating, field: tag_name}   # tag_name: text, constant Quality_Rating
  # /eip/setpoint_temp (Setpoint_Temp_data; 3143 messages, every 0.394 s); time-like, not measurements: timestamp
  # eip_setpoint_temp_value: {topic: /eip/setpoint_temp, field: value}   # value: constant 80
  # eip_setpoint_temp_tag_name: {topic: /eip/setpoint_temp, field: tag_name}   # tag_name: text, constant Setpoint_Temp
  # /eip/setpoint_pressure (Setpoint_Pressure_data; 3143 messages, every 0.393 s); time-like, not measurements: timestamp
  # eip_setpoint_pressure_value: {topic: /eip/setpoint_pressure, field: value}   # value: constant 15
  # eip_setpoint_pressure_tag_name: {topic: /eip/setpoint_pressure, field: tag_name}   # tag_name: text, constant Setpoint_Pressure
  # /eip/setpoint_flow (Setpoint_Flow_data; 3143 messages, every 0.392 s); time-like, not measurements: timestamp
  # eip_setpoint_flow_value: {topic: /eip/setpoint_flow, field: value}   # value: constant 55
  # eip_setpoint_flow_tag_name: {topic: /eip/setpoint_flow, field: tag_name}   # tag_name: text, constant Setpoint_Flow
  # /eip/tank_level_1 (Tank_Level_1_data; 3143 messages, every 0.393 s); time-like, not measurements: timestamp
  # eip_tank_level_1_value: {topic: /eip/tank_level_1, field: value}   # value (float64)
  # eip_tank_level_1_tag_name: {topic: /eip/tank_level_1, field: tag_name}   # tag_name: text, constant Tank_Level_1
  # /eip/tank_level_2 (Tank_Level_2_data; 3143 messages, every 0.393 s); time-like, not measurements: timestamp
  # eip_tank_level_2_value: {topic: /eip/tank_level_2, field: value}   # value (float64)
  # eip_tank_level_2_tag_name: {topic: /eip/tank_level_2, field: tag_name}   # tag_name: text, constant Tank_Level_2
  # /eip/tank_level_3 (Tank_Level_3_data; 3143 messages, every 0.395 s); time-like, not measurements: timestamp
  # eip_tank_level_3_value: {topic: /eip/tank_level_3, field: value}   # value (float64)
  # eip_tank_level_3_tag_name: {topic: /eip/tank_level_3, field: tag_name}   # tag_name: text, constant Tank_Level_3
  # /eip/tank_level_4 (Tank_Level_4_data; 3143 messages, every 0.396 s); time-like, not measurements: timestamp
  # eip_tank_level_4_value: {topic: /eip/tank_level_4, field: value}   # value (float64)
  # eip_tank_level_4_tag_name: {topic: /eip/tank_level_4, field: tag_name}   # tag_name: text, constant Tank_Level_4
  # /eip/sensor_1 (Sensor_1_data; 3143 messages, every 0.397 s); time-like, not measurements: timestamp
  # eip_sensor_1_value: {topic: /eip/sensor_1, field: value}   # value (float64)
  # eip_sensor_1_tag_name: {topic: /eip/sensor_1, field: tag_name}   # tag_name: text, constant Sensor_1
  # /eip/sensor_2 (Sensor_2_data; 3143 messages, every 0.399 s); time-like, not measurements: timestamp
  # eip_sensor_2_value: {topic: /eip/sensor_2, field: value}   # value (float64)
  # eip_sensor_2_tag_name: {topic: /eip/sensor_2, field: tag_name}   # tag_name: text, constant Sensor_2
  # /eip/sensor_3 (Sensor_3_data; 3143 messages, every 0.4 s); time-like, not measurements: timestamp
  # eip_sensor_3_value: {topic: /eip/sensor_3, field: value}   # value (float64)
  # eip_sensor_3_tag_name: {topic: /eip/sensor_3, field: tag_name}   # tag_name: text, constant Sensor_3
  # /eip/sensor_4 (Sensor_4_data; 3143 messages, every 0.401 s); time-like, not measurements: timestamp
  # eip_sensor_4_value: {topic: /eip/sensor_4, field: value}   # value (float64)
  # eip_sensor_4_tag_name: {topic: /eip/sensor_4, field: tag_name}   # tag_name: text, constant Sensor_4
  # /eip/motor_current (Motor_Current_data; 3143 messages, every 0.402 s); time-like, not measurements: timestamp
  # eip_motor_current_value: {topic: /eip/motor_current, field: value}   # value (float64)
  # eip_motor_current_tag_name: {topic: /eip/motor_current, field: tag_name}   # tag_name: text, constant Motor_Current
  # /eip/motor_voltage (Motor_Voltage_data; 3143 messages, every 0.405 s); time-like, not measurements: timestamp
  # eip_motor_voltage_value: {topic: /eip/motor_voltage, field: value}   # value (float64)
  # eip_motor_voltage_tag_name: {topic: /eip/motor_voltage, field: tag_name}   # tag_name: text, constant Motor_Voltage
  # /eip/motor_power (Motor_Power_data; 3143 messages, every 0.407 s); time-like, not measurements: timestamp
  # eip_motor_power_value: {topic: /eip/motor_power, field: value}   # value (float64)
  # eip_motor_power_tag_name: {topic: /eip/motor_power, field: tag_name}   # tag_name: text, constant Motor_Power
  # /eip/motor_temp (Motor_Temp_data; 3143 messages, every 0.408 s); time-like, not measurements: timestamp
  # eip_motor_temp_value: {topic: /eip/motor_temp, field: value}   # value (float64)
  # eip_motor_temp_tag_name: {topic: /eip/motor_temp, field: tag_name}   # tag_name: text, constant Motor_Temp

windows:
  whole: {}

metrics:
  eip_temperature_value_p99: {reducer: p99, signal: eip_temperature_value}
  eip_temperature_value_median: {reducer: median, signal: eip_temperature_value}
  eip_temperature_value_max: {reducer: max, signal: eip_temperature_value}
  eip_pressure_value_p99: {reducer: p99, signal: eip_pressure_value}
  eip_pressure_value_median: {reducer: median, signal: eip_pressure_value}
  eip_pressure_value_max: {reducer: max, signal: eip_pressure_value}
  eip_flow_rate_value_p99: {reducer: p99, signal: eip_flow_rate_value}
  eip_flow_rate_value_median: {reducer: median, signal: eip_flow_rate_value}
  eip_flow_rate_value_max: {reducer: max, signal: eip_flow_rate_value}
  eip_vibration_value_p99: {reducer: p99, signal: eip_vibration_value}
  eip_vibration_value_median: {reducer: median, signal: eip_vibration_value}
  eip_vibration_value_max: {reducer: max, signal: eip_vibration_value}
  eip_pump_speed_value_p99: {reducer: p99, signal: eip_pump_speed_value}
  eip_pump_speed_value_median: {reducer: median, signal: eip_pump_speed_value}
  eip_pump_speed_value_max: {reducer: max, signal: eip_pump_speed_value}
  eip_valve_position_value_p99: {reducer: p99, signal: eip_valve_position_value}
  eip_valve_position_value_median: {reducer: median, signal: eip_valve_position_value}
  eip_valve_position_value_max: {reducer: max, signal: eip_valve_position_value}

figures:
  eip_temperature_value: {kind: overlay, signal: eip_temperature_value}
  eip_pressure_value: {kind: overlay, signal: eip_pressure_value}
  eip_flow_rate_value: {kind: overlay, signal: eip_flow_rate_value}

outputs:
  root: logs
  summary: [eip_temperature_value_p99, eip_pressure_value_p99, eip_flow_rate_value_p99, eip_vibration_value_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: eip_temperature_value_p99, direction: lower}]}
