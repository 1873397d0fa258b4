gimbal_test(test_sil SOURCES test_sil.cpp LIBS gimbal_sil gimbal_cli_commands LABELS sil)
