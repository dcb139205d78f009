// STREAM-like triad, a peak-flop loop, and (one thread) read bandwidth and the latency of
// dependent loads from random cache lines against the working-set size: where the caches end
// and what a miss costs on this machine. gcc -O3 -march=native -fopenmp stream.c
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
  /* working-set sweep, one thread: streaming read, and a pointer chase over the set's cache
     lines in one random cycle (each load waits for the last: the full latency of a miss) */
  for(long mib=1; mib<=1024; mib*=4){
    long n=mib<<17; /* doubles */
    double *w=aligned_alloc(64,n*8); for(long i=0;i<n;i++) w[i]=i;
    int reps=(int)(4096/mib); if(reps<2) reps=2;
    double bt=1e9; long sum=0; const long *wl=(const long*)w; /* integer sum: vectorised, so the loads bind, not an add chain */
    for(int r=0;r<3;r++){ double t=now(); for(int k=0;k<reps;k++){ __asm__ volatile("" ::: "memory"); for(long i=0;i<n;i++) sum+=wl[i]; } t=now()-t; if(t<bt)bt=t; }
    long lines=n/8; long *perm=malloc(lines*sizeof(long)); for(long i=0;i<lines;i++) perm[i]=i;
    srand(1); for(long i=lines-1;i>0;i--){ long j=((long)rand()*RAND_MAX+rand())%(i+1); long x=perm[i]; perm[i]=perm[j]; perm[j]=x; }
    long *p=(long*)w; for(long i=0;i<lines;i++) p[perm[i]*8]=perm[(i+1)%lines]*8;
    long q=0, hops=20000000; double t=now(); for(long i=0;i<hops;i++) q=p[q]; t=now()-t;
    printf("working set %5ld MiB: read %5.1f GB/s, dependent random line load %6.1f ns%s\n", mib, (double)reps*n*8/bt/1e9, t/hops*1e9, (sum==-1||q==-1)?"!":"");
    free(perm); free(w);
  }
  return 0;
}
