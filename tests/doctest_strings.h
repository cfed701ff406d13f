// Included after <doctest/doctest.h> by every test source: doctest 2.4.9 prints a const char*
// in INFO and CHECK_MESSAGE as its address (its own switch for text does not compile), so
// names such as isa_name() and filter_name() would log as pointers.
#pragma once

#include <doctest/doctest.h>

namespace doctest {
template <>
struct StringMaker<const char*> {
    static String convert(const char* s) { return s ? String(s) : String("(null)"); }
};
template <>
struct StringMaker<char*> {
    static String convert(const char* s) { return s ? String(s) : String("(null)"); }
};
}  // namespace doctest
