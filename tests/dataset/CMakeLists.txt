segmap_add_test(test_dataset test_dataset_hdf5.cpp LIBS hdf5::hdf5_cpp hdf5::hdf5)
