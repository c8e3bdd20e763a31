#pragma once
// LibTorch's headers bring glog, whose CHECK macro would silently replace Catch's CHECK (a failing
// check then aborts the test binary). Include this first in tests that use LibTorch: torch, then
// Catch's own CHECK.
#include <torch/script.h>
#undef CHECK
#include <catch2/catch.hpp>
