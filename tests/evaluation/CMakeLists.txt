segmap_add_test(test_evaluation test_roc.cpp test_retrieval.cpp)
