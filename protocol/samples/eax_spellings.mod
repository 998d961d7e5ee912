MODULE ExternalAxes
  CONST jointtarget jA := [[1.5,2.5,3.5,4.5,35.5,6.5],[9E9,9E+09,9E+9,9e9,9e+09,9E9]];
  CONST jointtarget jTrack := [[-80,20,10,0,50,0],[3399.99,9E+09,9E+09,9E+09,9E+09,9E+09]];
  PROC main()
    MoveAbsJ [[80,-20,-10,0,-50,0],[ 1250.5 , 9e+09, 9E+9, 9e9, 9E9, 9e+09 ]], v100, fine, tool0;
    MoveExtJ [[0,0,0,0,0,0],[3400,9E9,9E9,9E9,9E9,9E9]], vrot50, fine;
    MoveAbsJ [[+12,-.5,5.,-245E-2,+1.5E1,3],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;
  ENDPROC
ENDMODULE
