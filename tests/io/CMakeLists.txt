rdesign_add_test(io_test json_cursor_test.cc LIBS rdesign::io)
