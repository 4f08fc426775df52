<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS defaults for every writer of the graph (interfaces.ros_env.configure_environment
     points FASTRTPS_DEFAULT_PROFILES_FILE here unless it is set). A reliable writer learns
     that its readers have a sample when it asks them, at its heartbeat: at Fast DDS's default
     period of 3 s a flush at exit (interfaces.ros.node.flush_publishers) waited up to 3 s,
     and a sample lost on the way was asked for again only that late. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="furuta_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
