// Exits 0 where the CPU running it has x86-64-v3 (AVX2, FMA, BMI2, ...): GrainflowArch.cmake.
int main() {
  return __builtin_cpu_supports("x86-64-v3") ? 0 : 1;
}
