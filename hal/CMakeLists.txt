# hal/: interfaces and backends arrive with the control loop (issue 3) and CAN (issue 4).
