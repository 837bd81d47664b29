.. Written by scripts/make_compiled_performance.py from benchmarks/compiled.json;
   do not edit by hand.

One run of ``fei2012``, 20 time units (s; ratio = fused / compiled):

==================  =====  ========  =====  ======  ===============
case                fused  compiled  ratio  target  straightforward
==================  =====  ========  =====  ======  ===============
sliding-nominal     1.19   0.0713    16.7   15      7.76           
adaptive-nominal    0.172  0.0103    16.6   15      0.907          
sliding-disturbed   2.57   0.156     16.5   10      27.3           
adaptive-disturbed  0.817  0.0586    13.9   10      9.74           
==================  =====  ========  =====  ======  ===============

First compiled run of each law in a fresh process (s): empty numba cache adaptive 10.1, sliding 14.3, composite 20.3; cached adaptive 0.26, sliding 0.05, composite 0.07.

======================================================  =====  ========  =======================================
study                                                   fused  compiled  ratio                                  
======================================================  =====  ========  =======================================
gyroctl simulate, sliding, 60 units, whole process (s)  9.65   2.21      straightforward 82.41: 37.3x (target 8)
Monte Carlo, sliding disturbed, 2 processes (runs/s)    0.640  8.749     13.7x (target 15)                      
design search, 142 runs of 100 units (s)                397.1  25.0      15.9x (target 10), same designs: True  
======================================================  =====  ========  =======================================

The machine's load average (1 minute) before and after each part of the benchmark, for the other work on the shared machine: compile s 0.1 to 0.7; single 0.7 to 0.9; monte carlo 0.9 to 1.4; profile 1.4 to 1.4; design search 1.4 to 1.0; scaling 1.0 to 1.2; process 1.2 to 1.1 (2 cores).

Where a compiled run's time goes (sliding-nominal, 20 units, ``odeint`` alone 0.066 s): 20876 right-hand sides x 1.61 us = 0.034 s (each call crosses from Fortran through Python into compiled code), 2470 Jacobians x 3.21 us = 0.008 s, LSODA itself and the crossings 0.025 s (in detail: ``benchmarks/PROFILE.md``).

Where a compiled run's time goes (adaptive-nominal, 20 units, ``odeint`` alone 0.008 s): 3029 right-hand sides x 1.28 us = 0.004 s (each call crosses from Fortran through Python into compiled code), 262 Jacobians x 2.00 us = 0.001 s, LSODA itself and the crossings 0.003 s (in detail: ``benchmarks/PROFILE.md``).

Time per run against the horizon (sliding, nominal) and against the number of hold intervals (sliding, disturbed, 20 units), and Monte Carlo throughput against the number of worker processes (sliding, disturbed, 20 units):

===  =========  ============  ==================
T    fused (s)  compiled (s)  compiled floor (s)
===  =========  ============  ==================
10   0.777      0.0427        0.0394            
20   1.19       0.0705        0.07              
50   2.49       0.146         0.152             
100  -          0.257         0.271             
200  -          0.444         0.468             
===  =========  ============  ==================

==============  =========  ============  ==================
hold intervals  fused (s)  compiled (s)  compiled floor (s)
==============  =========  ============  ==================
10              1.28       0.0767        0.0757            
20              1.38       0.0799        0.0791            
40              1.5        0.0881        0.0865            
100             1.88       0.115         0.111             
200             2.57       0.156         0.15              
400             3.82       0.236         0.224             
==============  =========  ============  ==================

The compiled floor is the compiled engine's solver calls alone, timed the same way (best of the same repeats, the same runs): ``odeint`` over each segment with the compiled right-hand side and Jacobian, the segments and their parameter vectors prepared before the clock starts. It leaves out what the engine does in Python around each segment (the parameter vector, the divergence verdict, the output signals, the result); it keeps LSODA and each call's crossing from Fortran into the kernels.

=======  ==============  =================
workers  fused (runs/s)  compiled (runs/s)
=======  ==============  =================
1        0.34            3.56             
2        0.645           4.98             
=======  ==============  =================

.. figure:: _static/performance/compiled_scaling.png
   :width: 100%

   Log-log: seconds per run against T and against the number of hold intervals, runs per second against workers; the dashed line is the compiled floor (above); the dotted lines grow in proportion (slope 1) from the compiled engine's first point.
