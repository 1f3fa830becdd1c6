gpmpc_add_test(test_qp LABELS qp
  SOURCES test_active_set_qp.cpp test_qp_limits_and_errors.cpp test_qp_kernels.cpp test_qp_cholesky.cpp test_qpseq_problems.cpp test_qpseq_reader.cpp
  LIBRARIES gpmpc::qpseq)
