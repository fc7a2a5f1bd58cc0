# Pathological but well-formed designs, answered clearly within their deadline (g++ build).
rdesign_add_test(robustness_pathological_test pathological_test.cc
  LIBS rdesign::designs LABELS robustness TIMEOUT 120)
