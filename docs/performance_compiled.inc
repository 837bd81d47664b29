.. Written by scripts/make_compiled_performance.py from benchmarks/compiled.json;
   do not edit by hand.

One run of ``fei2012``, 20 time units (s; ratio = fused / compiled):

==================  =====  ========  =====  ======  ===============
case                fused  compiled  ratio  target  straightforward
==================  =====  ========  =====  ======  ===============
sliding-nominal     1.26   0.0712    17.7   15      7.9            
adaptive-nominal    0.185  0.0107    17.3   15      0.956          
sliding-disturbed   2.59   0.158     16.4   10      27.3           
adaptive-disturbed  0.832  0.0593    14.0   10      9.97           
==================  =====  ========  =====  ======  ===============

First compiled run of each law in a fresh process (s): empty numba cache adaptive 10.1, sliding 13.2, composite 19.5; cached adaptive 0.19, sliding 0.05, composite 0.07.

==========================================================================  =====  ========  =======================================
study                                                                       fused  compiled  ratio                                  
==========================================================================  =====  ========  =======================================
gyroctl simulate, sliding, 60 units, whole process (s)                      8.87   2.35      straightforward 82.07: 34.9x (target 8)
Monte Carlo, sliding disturbed, 64 runs, 2 processes, forked pool (runs/s)  0.726  11.824    16.3x (target 15)                      
the compiled study again, on a spawned pool (runs/s)                        0.726  8.891     12.2x                                  
design search, 142 runs of 100 units (s)                                    403.0  24.7      16.3x (target 10), same designs: True  
==========================================================================  =====  ========  =======================================

The machine's load average (1 minute) before and after each part of the benchmark, for the other work on the shared machine: compile s 0.5 to 0.8; single 0.8 to 0.9; monte carlo 0.9 to 1.8; profile 1.8 to 1.8; design search 1.8 to 1.0; scaling 1.0 to 1.2; process 1.2 to 1.0 (2 cores).

Where a compiled run's time goes (sliding-nominal, 20 units, ``odeint`` alone 0.068 s): 20876 right-hand sides x 1.65 us = 0.034 s (each call crosses from Fortran through Python into compiled code), 2470 Jacobians x 3.17 us = 0.008 s, LSODA itself and the crossings 0.026 s (in detail: ``benchmarks/PROFILE.md``).

Where a compiled run's time goes (adaptive-nominal, 20 units, ``odeint`` alone 0.008 s): 3029 right-hand sides x 1.31 us = 0.004 s (each call crosses from Fortran through Python into compiled code), 262 Jacobians x 2.04 us = 0.001 s, LSODA itself and the crossings 0.003 s (in detail: ``benchmarks/PROFILE.md``).

Time per run against the horizon (sliding, nominal) and against the number of hold intervals (sliding, disturbed, 20 units), and Monte Carlo throughput against the number of worker processes (sliding, disturbed, 20 units):

===  =========  ============  ==================
T    fused (s)  compiled (s)  compiled floor (s)
===  =========  ============  ==================
10   0.746      0.0428        0.0399            
20   1.3        0.0736        0.0719            
50   2.68       0.151         0.156             
100  -          0.269         0.271             
200  -          0.424         0.455             
===  =========  ============  ==================

==============  =========  ============  ==================
hold intervals  fused (s)  compiled (s)  compiled floor (s)
==============  =========  ============  ==================
10              1.31       0.0787        0.0755            
20              1.41       0.082         0.0749            
40              1.5        0.0892        0.0858            
100             1.98       0.116         0.111             
200             2.59       0.158         0.149             
400             3.88       0.238         0.222             
==============  =========  ============  ==================

The compiled floor is the compiled engine's solver calls alone, timed the same way (best of the same repeats, the same runs): ``odeint`` over each segment with the compiled right-hand side and Jacobian, the segments and their parameter vectors prepared before the clock starts. It leaves out what the engine does in Python around each segment (the parameter vector, the divergence verdict, the output signals, the result); it keeps LSODA and each call's crossing from Fortran into the kernels.

=======  ==============  =================
workers  fused (runs/s)  compiled (runs/s)
=======  ==============  =================
1        0.368           6.01             
2        0.755           11.5             
=======  ==============  =================

.. figure:: _static/performance/compiled_scaling.png
   :width: 100%

   Log-log: seconds per run against T and against the number of hold intervals, runs per second against workers; the dashed line is the compiled floor (above); the dotted lines grow in proportion (slope 1) from the compiled engine's first point.
