// STREAM-like triad and a peak-flop loop. gcc -O3 -march=native -fopenmp stream.c
#include <stdio.h>
#include <stdlib.h>
#include <omp.h>
#define N (1<<25)  /* 32 Mi doubles = 256 MiB per array */
static double now(void){ return omp_get_wtime(); }
int main(void){
  double *a=aligned_alloc(64,N*8),*b=aligned_alloc(64,N*8),*c=aligned_alloc(64,N*8);
  #pragma omp parallel for
  for(long i=0;i<N;i++){a[i]=1;b[i]=2;c[i]=0;}
  double best_copy=1e9,best_triad=1e9;
  for(int r=0;r<7;r++){
    double t=now();
    #pragma omp parallel for
    for(long i=0;i<N;i++) c[i]=a[i];
    t=now()-t; if(t<best_copy)best_copy=t;
    t=now();
    #pragma omp parallel for
    for(long i=0;i<N;i++) a[i]=b[i]+3.0*c[i];
    t=now()-t; if(t<best_triad)best_triad=t;
  }
  printf("threads %d copy %.2f GB/s triad %.2f GB/s\n",omp_get_max_threads(),2.0*N*8/best_copy/1e9,3.0*N*8/best_triad/1e9);
  /* peak: independent FMA chains, 8 doubles wide */
  double best=1e9; long iters=200000000/omp_get_max_threads();
  for(int r=0;r<3;r++){
    double t=now();
    #pragma omp parallel
    {
      typedef double v8 __attribute__((vector_size(64)));
      v8 x0={1,1,1,1,1,1,1,1},x1=x0,x2=x0,x3=x0,x4=x0,x5=x0,x6=x0,x7=x0;
      v8 m={0.999999,0.999999,0.999999,0.999999,0.999999,0.999999,0.999999,0.999999},ad={1e-7,1e-7,1e-7,1e-7,1e-7,1e-7,1e-7,1e-7};
      for(long i=0;i<iters/8;i++){x0=x0*m+ad;x1=x1*m+ad;x2=x2*m+ad;x3=x3*m+ad;x4=x4*m+ad;x5=x5*m+ad;x6=x6*m+ad;x7=x7*m+ad;}
      v8 s=x0+x1+x2+x3+x4+x5+x6+x7; if(s[0]==12345.0)printf("x");
    }
    t=now()-t; if(t<best)best=t;
  }
  printf("peak FMA (AVX-512, 8 chains) %.1f GFLOP/s\n", 2.0*8*8*(iters/8)*omp_get_max_threads()/best/1e9);
  return 0;
}
