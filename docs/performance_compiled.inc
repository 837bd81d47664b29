.. Written by scripts/make_compiled_performance.py from benchmarks/compiled.json;
   do not edit by hand.

One run of ``fei2012``, 20 time units (s; ratio = fused / compiled):

==================  =====  ========  =====  ======  ===============
case                fused  compiled  ratio  target  straightforward
==================  =====  ========  =====  ======  ===============
sliding-nominal     1.33   0.106     12.5   15      9.87           
adaptive-nominal    0.283  0.0178    15.9   15      1.43           
sliding-disturbed   3.87   0.355     10.9   10      65.9           
adaptive-disturbed  2.54   0.142     17.9   10      24.5           
==================  =====  ========  =====  ======  ===============

First compiled run of each law in a fresh process (s): empty numba cache adaptive 18.8, sliding 3.7, composite 5.8; cached adaptive 0.37, sliding 0.06, composite 0.08.

======================================================  =====  ========  ========================================
study                                                   fused  compiled  ratio                                   
======================================================  =====  ========  ========================================
gyroctl simulate, sliding, 60 units, whole process (s)  25.32  6.11      straightforward 217.99: 35.7x (target 8)
Monte Carlo, sliding disturbed, 2 processes (runs/s)    0.205  3.527     17.2x (target 15)                       
design search, 12 runs of 100 units (s)                 22.8   2.8       8.3x (target 10), same designs: True    
======================================================  =====  ========  ========================================

Where a compiled run's time goes (sliding-nominal, 20 units, ``odeint`` alone 0.128 s): 20876 right-hand sides x 4.52 us = 0.094 s (each call crosses from Fortran through Python into compiled code), 2470 Jacobians x 4.19 us = 0.010 s, LSODA itself and the crossings 0.023 s.

Where a compiled run's time goes (adaptive-nominal, 20 units, ``odeint`` alone 0.027 s): 3029 right-hand sides x 3.54 us = 0.011 s (each call crosses from Fortran through Python into compiled code), 262 Jacobians x 2.97 us = 0.001 s, LSODA itself and the crossings 0.015 s.

Time per run against the horizon (sliding, nominal) and against the number of hold intervals (sliding, disturbed, 20 units), and Monte Carlo throughput against the number of worker processes (sliding, disturbed, 20 units):

===  =========  ============
T    fused (s)  compiled (s)
===  =========  ============
10   0.747      0.0593      
20   1.3        0.103       
50   3.85       0.221       
100  -          0.393       
200  -          0.764       
===  =========  ============

==============  =========  ============
hold intervals  fused (s)  compiled (s)
==============  =========  ============
10              1.52       0.144       
20              1.59       0.119       
40              1.52       0.142       
100             1.91       0.171       
200             2.59       0.232       
400             3.84       0.35        
==============  =========  ============

=======  ==============  =================
workers  fused (runs/s)  compiled (runs/s)
=======  ==============  =================
1        0.329           2.84             
2        0.575           1.83             
=======  ==============  =================

.. figure:: _static/performance/compiled_scaling.png
   :width: 100%

   Log-log: seconds per run against T and against the number of hold intervals, runs per second against workers; the dotted lines grow in proportion (slope 1) from the compiled engine's first point.
