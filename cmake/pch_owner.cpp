// The translation unit of the targets that own the executables' precompiled
// headers (CMakeLists.txt, "Precompiled headers"): nothing of its own.
int main() { return 0; }
